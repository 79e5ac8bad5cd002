// Small helpers the page's parts share for their sidebar controls.

/** The element with this id. */
export const $ = ( id ) => document.getElementById( id );

/**
 * Wraps an event handler so that what it throws, or the promise it returns rejects with, goes to
 * `onError` (a message on the page) instead of the console.
 */
export function guarded( onError ) {

	return ( fn ) => ( ...args ) => Promise.resolve().then( () => fn( ...args ) ).catch( ( e ) => onError( e ) );

}

/** Saves `blob` as a file named `name` through a temporary link; frees the URL after `keepMs`. */
export function saveBlob( blob, name, keepMs ) {

	const a = document.createElement( 'a' );
	a.href = URL.createObjectURL( blob );
	a.download = name;
	document.body.appendChild( a );
	a.click();
	a.remove();
	setTimeout( () => URL.revokeObjectURL( a.href ), keepMs );

}
