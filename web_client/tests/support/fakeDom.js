// Just enough of `document` for the page's parts to run in node: elements by id (made on first
// use), created elements, children, classList, listeners. installFakeDocument() sets it as
// globalThis.document; the returned function puts the old one back.

class FakeElement {

	constructor( tag, id = '' ) {

		this.tagName = tag.toUpperCase();
		this.id = id;
		this.children = [];
		this.parent = null;
		this.textContent = '';
		this.value = '';
		this.disabled = false;
		this.checked = false;
		this.className = '';
		this.style = {};
		this.dataset = {};
		this.listeners = new Map();
		this._classes = new Set();
		this._queried = new Map();
		const classes = this._classes;
		this.classList = {
			add: ( c ) => classes.add( c ),
			remove: ( c ) => classes.delete( c ),
			contains: ( c ) => classes.has( c ),
		};

	}

	get lastChild() {

		return this.children[ this.children.length - 1 ] || null;

	}

	appendChild( el ) {

		el.parent = this;
		this.children.push( el );
		return el;

	}

	prepend( el ) {

		el.parent = this;
		this.children.unshift( el );

	}

	remove() {

		if ( this.parent ) this.parent.children = this.parent.children.filter( ( c ) => c !== this );
		this.parent = null;

	}

	querySelector( selector ) {

		if ( ! this._queried.has( selector ) ) this._queried.set( selector, new FakeElement( 'input' ) );
		return this._queried.get( selector );

	}

	addEventListener( type, fn ) {

		if ( ! this.listeners.has( type ) ) this.listeners.set( type, [] );
		this.listeners.get( type ).push( fn );

	}

	/** Calls the listeners of `type` with `event` (default { target: this }); returns their results. */
	dispatch( type, event = { target: this } ) {

		return ( this.listeners.get( type ) || [] ).map( ( fn ) => fn( event ) );

	}

	click() {}

}

// Setting textContent clears the children, as in a browser.
Object.defineProperty( FakeElement.prototype, 'textContent', {
	get() {

		return this._text;

	},
	set( v ) {

		this._text = v;
		if ( this.children ) this.children = [];

	},
} );

export function installFakeDocument() {

	const elements = new Map();
	const doc = {
		body: new FakeElement( 'body' ),
		getElementById( id ) {

			if ( ! elements.has( id ) ) elements.set( id, new FakeElement( 'div', id ) );
			return elements.get( id );

		},
		createElement: ( tag ) => new FakeElement( tag ),
		querySelectorAll: () => [],
	};
	const old = globalThis.document;
	globalThis.document = doc;
	return () => {

		globalThis.document = old;

	};

}
