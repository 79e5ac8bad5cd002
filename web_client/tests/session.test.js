// The page's own logic kept out of the DOM: the session kept across reloads, the message
// lifecycle (scopes, short errors with details and hints) and the net guidance.

import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import { ApiError } from '../src/api/ApiClient.js';
import { Messages, errorHint, errorParts, shortText } from '../src/app/Messages.js';
import { farthestFromFeatures, netGuidance, netProblem } from '../src/features/guidance.js';
import { SESSION_KEY, SessionStore } from '../src/session/SessionStore.js';
import { installFakeDocument } from './support/fakeDom.js';

function memoryStorage( init = {} ) {

	const m = new Map( Object.entries( init ) );
	return {
		map: m,
		getItem: ( k ) => ( m.has( k ) ? m.get( k ) : null ),
		setItem: ( k, v ) => m.set( k, String( v ) ),
		removeItem: ( k ) => m.delete( k ),
	};

}

describe( 'SessionStore', () => {

	it( 'starts empty and keeps meshes, net, mode and job across instances (a reload)', () => {

		const storage = memoryStorage();
		const s = new SessionStore( storage );
		expect( s.state ).toEqual( { meshes: { a: null, b: null }, net: null, mode: 'single', job: null, morph: null } );
		s.update( { meshes: { a: 'ma' } } ).update( { meshes: { b: 'mb' } } );
		s.update( { net: { features: [ { a: 1, b: 2 } ], options: {} }, mode: 'pairs' } );
		s.update( { job: 'j1' } );
		const again = new SessionStore( storage );
		expect( again.state ).toEqual( { meshes: { a: 'ma', b: 'mb' }, net: { features: [ { a: 1, b: 2 } ], options: {} }, mode: 'pairs', job: 'j1', morph: null } );
		again.update( { job: null } );
		expect( new SessionStore( storage ).state.job ).toBe( null );

	} );

	it( 'reads a broken or foreign record as empty, and clear forgets', () => {

		expect( new SessionStore( memoryStorage( { [ SESSION_KEY ]: '{not json' } ) ).state.meshes ).toEqual( { a: null, b: null } );
		const odd = new SessionStore( memoryStorage( { [ SESSION_KEY ]: JSON.stringify( { meshes: { a: 3 }, net: { features: 'x' }, mode: 7, job: {}, morph: [ 'arap' ] } ) } ) );
		expect( odd.state ).toEqual( { meshes: { a: null, b: null }, net: null, mode: 'single', job: null, morph: null } );
		const storage = memoryStorage();
		const s = new SessionStore( storage ).update( { job: 'j' } );
		expect( storage.map.has( SESSION_KEY ) ).toBe( true );
		s.clear();
		expect( storage.map.has( SESSION_KEY ) ).toBe( false );
		expect( new SessionStore( null ).update( { job: 'j' } ).state.job ).toBe( 'j' ); // no storage: kept in memory only

	} );

	it( 'survives a storage that throws on write', () => {

		const storage = memoryStorage();
		storage.setItem = () => {

			throw new Error( 'QuotaExceededError' );

		};
		expect( () => new SessionStore( storage ).update( { mode: 'loop' } ) ).not.toThrow();

	} );

} );

describe( 'Messages', () => {

	let restore;
	beforeEach( () => {

		restore = installFakeDocument();

	} );
	afterEach( () => restore() );

	it( 'drops exactly the scopes (and kinds) a change makes stale', () => {

		const m = new Messages( document.getElementById( 'messages' ) );
		m.show( 'uploaded', 'info', { scope: 'mesh' } );
		m.show( 'preview failed', 'error', { scope: 'net' } );
		m.show( '8 patches', 'info', { scope: 'decompose' } );
		m.show( 'a patch is thin', 'warn', { scope: 'decompose' } );
		m.show( 'job failed', 'error', { scope: 'job' } );
		m.show( 'morph ready', 'info', { scope: 'job' } );
		// Run: its own messages go, the decomposition's warning stays.
		m.clearScopes( [ 'job' ] );
		expect( m.items.map( ( x ) => x.scope + ':' + x.kind ) ).toEqual( [ 'decompose:warn', 'decompose:info', 'net:error', 'mesh:info' ] );
		// An edit of the net: net and decomposition messages go, the upload note stays.
		m.clearScopes( [ 'net', 'decompose' ] );
		expect( m.items.map( ( x ) => x.scope ) ).toEqual( [ 'mesh' ] );
		expect( document.getElementById( 'messages' ).children.length ).toBe( 1 );
		m.show( 'err', 'error', { scope: 'job' } );
		m.show( 'note', 'info', { scope: 'job' } );
		m.clearScopes( [ 'job' ], [ 'error' ] );
		expect( m.items.map( ( x ) => x.kind ) ).toEqual( [ 'info', 'info' ] );

	} );

	it( 'keeps at most six and puts the full text under a details disclosure', () => {

		const m = new Messages( document.getElementById( 'messages' ) );
		for ( let k = 0; k < 8; k ++ ) m.show( 'm' + k, 'info' );
		expect( m.items.length ).toBe( 6 );
		const long = 'cannot complete the net: the 8 features do not cut the surface into triangular patches (the Voronoi cells of 2 and 5 share no triangle; A alone: ...; B alone: ...)';
		const el = m.showError( new ApiError( 422, 'invalid_features', long, { features: 8, reason: 'x' } ), 'decompose' );
		const [ line, details ] = el.children;
		expect( line.textContent ).toMatch( /^cannot complete the net: the 8 features do not cut the surface into triangular patches A region has too few features/ );
		expect( details.tagName ).toBe( 'DETAILS' );
		expect( details.children[ 0 ].textContent ).toBe( 'details' );
		expect( details.children[ 1 ].textContent ).toContain( long + '  [invalid_features, HTTP 422]' );
		expect( details.children[ 1 ].textContent ).toContain( '"reason":"x"' );
		// A short error needs no disclosure.
		expect( m.showError( new Error( 'Choose or upload both meshes first.' ) ).children.length ).toBe( 1 );

	} );

	it( 'shortens long errors and says what to do for the net errors it knows', () => {

		expect( shortText( 'short one' ) ).toBe( 'short one' );
		expect( shortText( 'x'.repeat( 400 ) ).length ).toBeLessThanOrEqual( 150 );
		expect( errorHint( { message: 'chains: the net has no chains' } ) ).toMatch( /second feature pair and a chain.*pairs only.*at least 3/ );
		expect( errorHint( { message: 'net completion needs at least 7 features on a genus-1 surface, got 4' } ) ).toMatch( /at least 7.*hole.*both sides/ );
		expect( errorHint( { message: 'cannot cut the handle through the 8 features: no cycle' } ) ).toMatch( /markers.*hole/ );
		expect( errorHint( { message: 'something else' } ) ).toBe( null );
		expect( errorParts( new Error( 'Upload of junk.obj failed: not a mesh' ) ) ).toEqual( { text: 'Upload of junk.obj failed: not a mesh', hint: null, detail: null } );

	} );

} );

describe( 'net guidance', () => {

	it( 'says before a try what genus 0 and genus 1 need', () => {

		expect( netGuidance( {} ).text ).toMatch( /Choose or upload/ );
		expect( netGuidance( { genus: { a: 0, b: 1 } } ) ).toMatchObject( { level: 'warn' } );
		expect( netGuidance( { genus: { a: 0, b: 1 } } ).text ).toMatch( /genus 0, B genus 1/ );
		const g1 = netGuidance( { genus: { a: 1, b: 1 }, mode: 'pairs', features: 4 } ).text;
		expect( g1 ).toMatch( /at least 7/ );
		expect( g1 ).toMatch( /around the hole/ );
		expect( g1 ).toMatch( /top and the bottom/ );
		expect( g1 ).toMatch( /3 more/ );
		expect( netGuidance( { genus: { a: 1, b: 1 }, mode: 'single' } ).text ).toMatch( /use pairs only/ );
		expect( netGuidance( { genus: { a: 0, b: 0 }, mode: 'pairs', features: 1 } ).text ).toMatch( /at least 3/ );
		expect( netGuidance( { genus: { a: 0, b: 0 }, mode: 'single', features: 1 } ).text ).toMatch( /at least 2 feature pairs/ );
		expect( netGuidance( { genus: { a: 0, b: 0 }, mode: 'single', features: 2, chains: 1 } ).text ).toMatch( /Decompose/ );
		// after a decomposition the next step is Run, not Decompose again
		expect( netGuidance( { genus: { a: 0, b: 0 }, mode: 'single', features: 6, chains: 12, decomposed: true } ).text ).toMatch( /Run computes the morph/ );

	} );

	it( 'refuses, with what to do, the nets the server would refuse', () => {

		expect( netProblem( { genus: 0, features: 1, chains: 0 } ) ).toMatch( /no chains: add a second feature pair/ );
		expect( netProblem( { genus: 0, features: 2, chains: 1 } ) ).toBe( null );
		expect( netProblem( { genus: 1, pairsOnly: true, features: 4 } ) ).toMatch( /at least 7 features on genus 1, the net has 4: .*hole/ );
		expect( netProblem( { genus: 0, pairsOnly: true, features: 3 } ) ).toBe( null );

	} );

	it( 'finds the vertex farthest from every feature', () => {

		const line = [ 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 10, 0, 0 ];
		expect( farthestFromFeatures( line, [ 0 ] ) ).toBe( 4 );
		expect( farthestFromFeatures( line, [ 4, 0 ] ) ).toBe( 3 );
		expect( farthestFromFeatures( line, [] ) ).toBe( - 1 );
		expect( farthestFromFeatures( line, [ 99, [ 1, 2, 3 ] ] ) ).toBe( - 1 );

	} );

} );
